"""``sim_node``: the simulated arm on the ROS graph (``ros2 run arm_sim sim_node``).

Topics
  publishes ``/joint_states`` (sensor_msgs/JointState: joint1..N position, velocity, effort =
  the applied torque, 0 on passive joints), ``/clock`` (rosgraph_msgs/Clock, when
  ``publish_clock`` or ``lockstep``) and ``~/energy`` (std_msgs/Float64MultiArray [E, E - E0]
  at ``energy_rate_hz``);
  subscribes ``/effort_controller/commands`` (std_msgs/Float64MultiArray, the ros2_control
  forward-command convention: ``data`` holds one torque per *active* joint in joint order, the
  layout is ignored; a wrong length, NaN or inf is rejected with a warning).
Services
  ``~/reset`` (std_srvs/Trigger), ``~/set_state`` (arm_interfaces/SetState), ``~/pause``
  (std_srvs/SetBool), ``~/step`` (std_srvs/Trigger, one period while paused).

/joint_states goes out pre-serialized and commands are read from raw samples
(:mod:`arm_tools.wire`): a message object per step costs more than the step. On the way out
(SIGINT/SIGTERM) a statistics line is logged: steps/s, real-time factor, late and skipped
periods, state -> command latency. Everything that is not message translation lives
elsewhere: the parameters in :mod:`arm_sim.parameters` (one table; every plant option of
``arm_model.plant.PlantConfig`` is a parameter), the command checks, watchdog, lockstep gate
and real-time schedule in :mod:`arm_sim.schedule`, the physics in ``arm_model.plant``.
"""

from __future__ import annotations

import array
import math
import time
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
from arm_interfaces.srv import SetState
from arm_model import ArmModel
from arm_tools.node_main import run_node
from arm_tools.node_parameters import declare_parameters, refuse_unknown_overrides
from arm_tools.topics import CLOCK, COMMANDS, JOINT_STATES
from arm_tools.wire import Float64ArrayCodec, JointStateEncoder
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from arm_sim.errors import CommandError, SimError
from arm_sim.parameters import (
    PARAMETERS,
    SPECS,
    WHERE,
    plant_config,
    read,
    sim_settings,
)
from arm_sim.schedule import LockstepGate, RealTimeSchedule, SimulatedArm

HISTORY_DEPTH = 10000   # samples: > 3 s of states at the lockstep graph's speed
WAITING_LOG_S = 5.0     # lockstep before t = 0: say what the sim waits for this often


def _stamp(t_ns: int) -> Time:
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


class SimNode(Node):
    def __init__(self, **node_options: Any) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) for composition
        super().__init__("sim_node", **node_options)
        given = declare_parameters(self, PARAMETERS)
        refuse_unknown_overrides(self, WHERE)
        values = read(given)
        model = ArmModel.from_source(values["model"])
        settings = sim_settings(values, model)
        self.arm = SimulatedArm(model, plant_config(values, model), settings)
        self._start_values = values
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.names = [f"joint{i + 1}" for i in range(self.arm.n)]
        self.lockstep = settings.lockstep
        self.sim_stamps = self.lockstep or settings.publish_clock
        self.start_subscribers = settings.start_subscribers
        rate = settings.energy_rate_hz
        self.energy_every = 0 if rate <= 0 else max(1, round(settings.rate_hz / rate))
        rate = settings.clock_rate_hz
        self.clock_every = 1 if rate <= 0 else max(1, round(settings.rate_hz / rate))
        self.encoder = JointStateEncoder(self.names)
        self.commands = Float64ArrayCodec()
        self.schedule = RealTimeSchedule(settings.period)
        self._stamp0 = 0       # node clock at t = 0 when stamps are not sim time
        # Published state -> next command arrival (wall s), for the statistics line.
        self._published_at = math.nan
        self.latencies: list[float] = []
        self._wall_start = math.nan
        self.paused = False
        self.started = not self.lockstep
        self.rejected = 0
        self._matched_at = math.inf
        self._waiting_said = -math.inf
        self._last_reject_warning = -math.inf

        # Reliable with a deep writer history: a sample Fast DDS dropped on the way to a lagging
        # reader is re-sent only after the next heartbeat (up to ~3 s), so the history must
        # still hold it then (a hole of 40 states in a bag was seen with depth 1000).
        deep = QoSProfile(depth=HISTORY_DEPTH)
        self.joint_pub = self.create_publisher(JointState, JOINT_STATES, deep)
        self.clock_pub = (self.create_publisher(Clock, CLOCK, deep)
                          if self.sim_stamps else None)
        self.energy_pub = self.create_publisher(Float64MultiArray, "~/energy", 10)
        # forward_command_controller subscribes with SystemDefaultsQoS (reliable, keep last 1).
        self.create_subscription(Float64MultiArray, COMMANDS, self._on_command,
                                 QoSProfile(depth=1), raw=True)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.create_service(SetState, "~/set_state", self._on_set_state)
        self.create_service(SetBool, "~/pause", self._on_pause)
        self.create_service(Trigger, "~/step", self._on_step)
        self.gate = LockstepGate(settings.lockstep_timeout, settings.period)
        self.create_timer(settings.period, self._on_timer)
        self.get_logger().info(
            f"{model.params.name}: {self.arm.n} joints, active {list(model.active_joints)}, "
            f"{settings.rate_hz:g} Hz, {settings.substeps} RK4 step(s) per period, "
            f"{'lockstep' if self.lockstep else 'real time'}")
        if not self.lockstep:
            self._wall_start = time.monotonic()
            self._stamp0 = self.get_clock().now().nanoseconds
            self.schedule.restart(self._wall_start, 0)
            self._publish()

    def on_exit(self) -> None:
        """The statistics line, once, on the way out (after a signal too)."""
        if self.started:
            self.get_logger().info(self.statistics())

    def _subscribers(self) -> int:
        return int(self.joint_pub.get_subscription_count())

    def statistics(self) -> str:
        wall = time.monotonic() - self._wall_start
        steps = self.arm.steps
        lat = sorted(self.latencies)
        if lat:
            p50 = lat[len(lat) // 2] * 1e6
            p99 = lat[min(len(lat) - 1, int(0.99 * len(lat)))] * 1e6
            latency = f"latency p50 {p50:.0f} us p99 {p99:.0f} us ({len(lat)} commands)"
        else:
            latency = "latency: no commands"
        return (f"{steps} steps ({self.arm.t:.3f} s sim time) in {wall:.3f} s wall: "
                f"{steps / wall if wall > 0 else 0:.0f} steps/s, real-time factor "
                f"{self.arm.t / wall if wall > 0 else 0:.2f}, late periods "
                f"{self.schedule.late}, skipped periods {self.schedule.skipped}, rejected "
                f"commands {self.rejected}, state->command {latency}")

    # -- publishing -----------------------------------------------------------------
    def _publish(self) -> None:
        arm = self.arm
        t_ns = arm.t_ns + (0 if self.sim_stamps else self._stamp0)
        if self.clock_pub is not None and arm.steps % self.clock_every == 0:
            self.clock_pub.publish(Clock(clock=_stamp(t_ns)))
        q, dq = arm.measurement()
        # Pre-serialized JointState (arm_tools.wire): message objects cost more than the step.
        self.joint_pub.publish(self.encoder.encode(t_ns, q, dq, arm.plant.applied))
        if self.energy_every and arm.steps % self.energy_every == 0:
            self.energy_pub.publish(Float64MultiArray(data=list(arm.energy())))
        self._published_at = time.monotonic()
        if self.lockstep:
            self.gate.published(self._published_at)

    def _advance(self) -> None:
        logger = self.get_logger()
        if self.lockstep:
            message = self.gate.stepping()
            if message:
                logger.warning(message)
        for warning in self.arm.step():
            logger.warning(warning)
        self._publish()

    # -- callbacks ------------------------------------------------------------------
    def _on_set_parameters(self, params: list[Parameter]) -> SetParametersResult:
        """Parameters are read once at start-up: a change at run time is refused (a NOT_SET
        value would undeclare it), with the range it breaks when it is out of range."""
        reasons = []
        model = self.arm.model
        for param in params:
            spec = SPECS.get(param.name)
            if spec is None:
                continue
            value = param.value
            value = list(value) if isinstance(value, array.array) else value
            try:
                values = read({**self._start_values, param.name: value})
                sim_settings(values, model)
                plant_config(values, model)
                problem = ""
            except (ValueError, TypeError) as exc:
                problem = f"{exc}; "
            reasons.append(f"parameter {param.name} ({spec.description}): {problem}"
                           "read at start-up only; restart sim_node with "
                           f"--ros-args -p {param.name}:=VALUE to change it")
        return SetParametersResult(successful=not reasons, reason="; ".join(reasons))

    def _on_timer(self) -> None:
        if self.paused:
            return
        now = time.monotonic()
        if not self.lockstep:
            for _ in range(self.schedule.due(now, self.arm.steps)):
                self._advance()
            return
        if not self.started:
            # Lockstep starts once the controller (and recorder) listen, so t = 0 is seen;
            # the writer sees a match before the reader side does, hence the extra half second.
            subscribers = self._subscribers()
            if (subscribers < self.start_subscribers
                    and now - self._waiting_said >= WAITING_LOG_S):   # at once, then every 5 s
                self._waiting_said = now
                self.get_logger().info(
                    f"lockstep: waiting for {self.start_subscribers} /joint_states "
                    f"subscriber(s) before t = 0 (start_subscribers; {subscribers} now)")
            if subscribers < self.start_subscribers:
                self._matched_at = math.inf
            elif self._matched_at == math.inf:
                self._matched_at = now
            elif now - self._matched_at >= 0.5:
                self.started = True
                self._wall_start = now
                self._publish()
            return
        if self.gate.ready(now):
            self._advance()

    def _on_command(self, data: bytes) -> None:
        if len(self.latencies) < 1_000_000 and not math.isnan(self._published_at):
            self.latencies.append(time.monotonic() - self._published_at)
            self._published_at = math.nan    # only the first command after each state
        try:
            self.arm.set_command(self.commands.decode(data))
        except CommandError as exc:
            self.rejected += 1
            now = time.monotonic()
            if now - self._last_reject_warning >= 1.0:  # throttled: a bad publisher floods
                self._last_reject_warning = now
                self.get_logger().warning(
                    f"rejected command on {COMMANDS} ({self.rejected} so far): {exc}")
            return
        if self.lockstep and self.started:
            if self.gate.command_arrived():
                self.get_logger().info("lockstep: commands are back; stepping in lockstep")
            if not self.paused:
                self._advance()

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        self.arm.reset()
        if self.started:
            self._publish()
        response.success = True
        response.message = f"reset to {list(self.arm.initial)} at t = {self.arm.t:.3f} s"
        return response

    def _on_set_state(self, request: SetState.Request, response: SetState.Response
                      ) -> SetState.Response:
        try:
            self.arm.set_state(list(request.position), list(request.velocity))
        except SimError as exc:
            response.success = False
            response.message = str(exc)
            return response
        if self.started:
            self._publish()
        response.success = True
        response.message = f"state set at t = {self.arm.t:.3f} s"
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response
                  ) -> SetBool.Response:
        if self.paused and not request.data:
            self.schedule.restart(time.monotonic(), self.arm.steps)   # no catch-up burst
        self.paused = bool(request.data)
        response.success = True
        response.message = "paused" if self.paused else "running"
        return response

    def _on_step(self, request: Trigger.Request, response: Trigger.Response
                 ) -> Trigger.Response:
        if not self.paused:
            response.success = False
            response.message = "not paused: call ~/pause with data: true first"
            return response
        self._advance()
        response.success = True
        response.message = f"stepped to t = {self.arm.t:.6f} s"
        return response


def main(args: list[str] | None = None) -> int:
    # SimError and arm_model errors (bad parameters): exit code 2
    return run_node(SimNode, args, "sim_node", on_exit=SimNode.on_exit)


if __name__ == "__main__":
    raise SystemExit(main())
