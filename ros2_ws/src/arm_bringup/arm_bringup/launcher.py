"""``armctl launch <pkg> <graph>``: the project's launcher of a graph of :mod:`arm_bringup.graph`.

Each node runs as its own process (the ``ros2 run`` layout, own process group, logs in
``OUT/logs/<node>.log``) with the graph's parameters file plus ``--set NODE.PARAM=VALUE``
overrides; with ``--compose`` all nodes run in one process (``graph_container``, one executor,
log ``OUT/logs/graph_container.log``) with those merged into ``OUT/params.yaml``. Discovery
stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless the caller set a
range. The run ends when the recorder stops (balance held for ``--hold`` s or
``max_sim_time``), when ``--timeout`` s of wall time pass, on Ctrl-C, or when a node dies;
then ``OUT/summary.json`` (``armctl episode``'s bag keys) and PNG plots are made from the bag.

Exit codes, the same rule as ``armctl episode``: 0 when the run completed (the recorder's stop
rule ended it) and its bag and summary are written, whether or not the arm balanced (the
summary's ``balanced`` says, and the printed headline); 1 when it could not complete (a node
died, ``--timeout``, Ctrl-C); 2 for bad arguments, a node refusing its parameters included.

``--realtime`` runs the sim in real time at 1 kHz instead of lockstep (the recorder still
records, commands stamped with the newest state's time): for watching the run live, e.g. with
``--view``; lockstep runs several times faster than real time.

``--view [--view-port P]`` also starts ``armctl view`` (:mod:`arm_bringup.live_view`, the
Foxglove WebSocket server on 127.0.0.1:P, log ``OUT/logs/view.log``) as one more process of
the group, with the sim's model and torque limits. In lockstep the sim then waits for one more
``/joint_states`` subscriber before t = 0, so the view cannot stand in for the recorder or the
controller (the bag still starts at t = 0).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml
from arm_experiments.bag_report import HEADLINE, report
from arm_model import ArmModel
from arm_sim import parameters as sim_parameters
from arm_tools.launch import ProcessGroup, local_discovery, node_command
from arm_tools.parameter_specs import nearest_name

from arm_bringup.graph import GRAPHS, PACKAGE, NodeSpec, check_parameter, params_file

CONTAINER = "graph_container"   # arm_bringup.compose
REALTIME_SIM = ["lockstep:=false", "rate_hz:=1000.0"]   # --realtime
EXIT_USAGE = 2                   # a node's exit code for bad parameters (arm_tools.node_main)
# rclpy's console format: [LEVEL] [time] [logger]: message
_LOGGED_ERROR = re.compile(r"^\[(?:ERROR|FATAL)\] \[[^\]]*\] \[[^\]]*\]: (.*)$")
VIEW = "view"                    # armctl view, with --view


def _overrides(items: list[str] | None, graph: tuple[NodeSpec, ...]) -> dict[str, list[str]]:
    """``--set NODE.PARAM=VALUE`` as ``-p PARAM:=VALUE`` per node, each checked against the
    node's parameter table first (name, type, range): ValueError naming it, nothing started."""
    specs = {spec.name: spec for spec in graph}
    out: dict[str, list[str]] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        node, dot, param = key.partition(".")
        if not sep or not dot or not param:
            raise ValueError(f"--set takes NODE.PARAM=VALUE (got {item!r})")
        if node not in specs:
            near = nearest_name(node, specs)
            hint = f"; did you mean {near!r}?" if near else ""
            raise ValueError(f"--set {item!r}: unknown node {node!r}{hint} Nodes: "
                             f"{sorted(specs)}")
        try:
            parsed = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise ValueError(f"--set {item!r}: cannot parse {value!r} as YAML") from exc
        try:
            check_parameter(specs[node], param, parsed)
        except ValueError as exc:
            raise ValueError(f"--set {item!r}: {exc}") from exc
        out.setdefault(node, []).append(f"{param}:={value}")
    return out


def _flatten(section: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{lai2011: {eta1: 0.58}}`` -> ``{"lai2011.eta1": 0.58}`` (ROS parameter names)."""
    out: dict[str, Any] = {}
    for key, value in section.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def check_params_file(path: Path, graph: tuple[NodeSpec, ...]) -> None:
    """Every parameter of the graph's file is one of its node's (the nodes check it again)."""
    data = yaml.safe_load(path.read_text()) or {}
    for spec in graph:
        section = (data.get(spec.name) or {}).get("ros__parameters") or {}
        for name, value in _flatten(section).items():
            try:
                check_parameter(spec, name, value)
            except ValueError as exc:
                raise ValueError(f"{path}: {exc}") from exc


def _node_params(path: Path, node: str, extra: list[str]) -> dict[str, Any]:
    """The node's parameters as the launch gives them (file section, then --set)."""
    data = yaml.safe_load(path.read_text()) or {}
    params = dict((data.get(node) or {}).get("ros__parameters") or {})
    for assignment in extra:
        name, _, value = assignment.partition(":=")
        target = params
        *parents, leaf = name.split(".")
        for parent in parents:
            target = target.setdefault(parent, {})
        target[leaf] = yaml.safe_load(value)
    return params


def _sim_factor(log: Path, fallback: float) -> float:
    found = re.findall(r"real-time factor ([\d.]+)", log.read_text()) if log.exists() else []
    return float(found[-1]) if found else fallback


def error_line(log: Path) -> str:
    """Why a node died, from its log: its last ERROR/FATAL message (without rclpy's level,
    time and name prefix), else the last line of a traceback, else its last line."""
    lines = [line.strip() for line in
             (log.read_text(errors="replace").splitlines() if log.exists() else [])]
    lines = [line for line in lines if line]
    for line in reversed(lines):
        found = _LOGGED_ERROR.match(line)
        if found:
            return found.group(1)
    return lines[-1] if lines else "(its log is empty)"


def view_command(port: int, sim: dict[str, Any]) -> list[str]:
    """``armctl view`` for the graph: the sim's model (energy) and torque limits (commands)."""
    argv = [sys.executable, "-m", "arm_tools.cli", "view", "--port", str(port),
            "--model", str(sim.get("model", "lai2011_table1"))]
    limits = sim.get("torque_limits") or None
    if limits:
        argv += ["--torque-limit", ",".join(str(float(v)) for v in limits)]
    return argv


def run_graph(package: str, graph_name: str, out: Path, timeout_s: float, hold_s: float | None,
              sets: list[str] | None = None, plots: bool = True, compose: bool = False,
              view_port: int | None = None, realtime: bool = False) -> int:
    if package != PACKAGE or graph_name not in GRAPHS:
        raise ValueError(f"no graph {graph_name!r} in package {package!r}; known: "
                         f"{[f'{PACKAGE} {g}' for g in GRAPHS]}")
    if not (timeout_s > 0):
        raise ValueError(f"--timeout must be > 0 s (got {timeout_s})")
    if hold_s is not None and not (hold_s >= 0):
        raise ValueError(f"--hold must be >= 0 s (got {hold_s})")
    if view_port is not None and not (0 <= view_port <= 65535):
        raise ValueError(f"--view-port must be in 0..65535 (got {view_port}; 0 picks a free "
                         f"port, named in logs/view.log)")
    graph = GRAPHS[graph_name]
    out = Path(out)
    bag_dir = out / "bag"
    if bag_dir.exists():
        raise ValueError(f"output bag {str(bag_dir)!r} already exists: choose a new --out")
    extra = _overrides(sets, graph)
    params = params_file(graph_name)
    check_params_file(params, graph)
    (out / "logs").mkdir(parents=True, exist_ok=True)
    recorder = next(spec for spec in graph if spec.ends_run)
    extra.setdefault(recorder.name, []).insert(0, f"output:={bag_dir.resolve()}")
    if hold_s is not None:
        extra[recorder.name].append(f"hold_s:={hold_s}")
    if realtime:
        # The sim steps on the wall clock; the recorder pairs each command with the newest
        # state (the controller may skip states in real time). --set values still win.
        extra.setdefault("sim_node", [])[:0] = REALTIME_SIM
        extra[recorder.name].insert(0, "pair_commands:=false")
    if view_port is not None:
        sim0 = _node_params(params, "sim_node", extra.get("sim_node", []))
        if sim0.get("lockstep"):
            waited = int(sim0.get("start_subscribers", 1))
            extra.setdefault("sim_node", []).append(f"start_subscribers:={waited + 1}")
    env = local_discovery(os.environ)   # LOCALHOST unless the user chose a range
    env.setdefault("PYTHONUNBUFFERED", "1")

    logs: list[Any] = []
    popens: dict[str, subprocess.Popen[Any]] = {}
    started = time.monotonic()
    outcome = "timeout"
    sim_log = out / "logs" / "sim_node.log"
    with ProcessGroup(env) as group:
        if compose:
            # One process: the graph file with the --set values merged in, read by every node.
            merged = out / "params.yaml"
            merged.write_text(yaml.safe_dump({
                spec.name: {"ros__parameters": _node_params(params, spec.name,
                                                            extra.get(spec.name, []))}
                for spec in graph}, sort_keys=False))
            sim_log = out / "logs" / f"{CONTAINER}.log"
            log = open(sim_log, "w")  # noqa: SIM115 - closed below
            logs.append(log)
            argv = node_command(PACKAGE, CONTAINER, [graph_name, "--ros-args", "--params-file",
                                                     str(merged)])
            popens[CONTAINER] = group.start(CONTAINER, argv, stdout=log, stderr=log)
            names = [f"{CONTAINER}({', '.join(s.name for s in graph)})"]
        else:
            for spec in graph:
                log = open(out / "logs" / f"{spec.name}.log", "w")  # noqa: SIM115 - closed below
                logs.append(log)
                argv = node_command(spec.package, spec.executable,
                                    ["--ros-args", "-r", f"__node:={spec.name}",
                                     "--params-file", str(params),
                                     *[a for p in extra.get(spec.name, []) for a in ("-p", p)]])
                popens[spec.name] = group.start(spec.name, argv, stdout=log, stderr=log)
            names = [s.name for s in graph]
        if view_port is not None:
            log = open(out / "logs" / f"{VIEW}.log", "w")  # noqa: SIM115 - closed below
            logs.append(log)
            sim_now = _node_params(params, "sim_node", extra.get("sim_node", []))
            popens[VIEW] = group.start(VIEW, view_command(view_port, sim_now), stdout=log,
                                       stderr=log)
            names.append(VIEW)
        print(f"armctl launch: started {names} (logs in {out / 'logs'})", flush=True)
        ender = CONTAINER if compose else recorder.name
        dead: tuple[str, int | None] | None = None
        try:
            first = group.wait_any(timeout_s)
            code = None if first is None else group.returncodes()[first]
            if first is None:
                outcome = f"--timeout {timeout_s:g} s reached"
            elif first == ender and code == 0:
                outcome = "recorder finished"
            else:
                outcome = f"{first!r} exited with code {code}"
                dead = (first, code)
        except KeyboardInterrupt:
            outcome = "interrupted"
        if ender in group.running():
            # The recorder first, so it writes what it holds before the others go away.
            proc = popens[ender]
            os.killpg(proc.pid, signal.SIGINT)
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(10.0)      # stop_all escalates if it hangs
    for log in logs:
        log.close()
    wall = time.monotonic() - started
    # The wall time includes starting and stopping the nodes: not the --timeout itself.
    print(f"armctl launch: {outcome}; {wall:.1f} s in all, starting and stopping included",
          flush=True)
    if dead is not None:
        name, code = dead
        log_path = out / "logs" / f"{CONTAINER if compose else name}.log"
        why = f"{name}: {error_line(log_path)} (log {log_path})"
        if code == EXIT_USAGE:     # the node refused its parameters: nothing ran
            print(f"armctl: error: {why}", file=sys.stderr, flush=True)
            return EXIT_USAGE
        print(f"armctl launch: {why}", flush=True)
    if not (bag_dir / "metadata.yaml").exists():
        print(f"armctl launch: no bag was written; see {out / 'logs'}", flush=True)
        return 1
    sim = _node_params(params, "sim_node", extra.get("sim_node", []))
    ctrl = _node_params(params, "swingup", extra.get("swingup", []))
    # The sim's own reading of its parameters: the plant it simulated, its timing.
    values = sim_parameters.read(sim)
    model = ArmModel.from_source(values["model"])
    settings = sim_parameters.sim_settings(values, model)
    plant = sim_parameters.plant_config(values, model)
    limits = (plant.torque_limits if plant.torque_limits is not None
              and all(math.isfinite(v) for v in plant.torque_limits) else None)
    summary, pngs = report(bag_dir, out, model, torque_limits=limits, plots=plots)
    name = str(ctrl.get("controller", "lai2011"))

    from arm_experiments.episode import write_json

    summary.update({
        "x0": list(settings.initial_state), "model": model.params.name,
        "plant": plant.summary(),           # the episode's plant keys
        "controller": name, "parameters": ctrl.get(name, {}),
        "controller_torque_limits": ctrl.get("torque_limits") or None,
        "dt": settings.dt, "control_dt": settings.period,
        "diverged_at": None, "wall_time_s": wall,
        # The sim's own count (its statistics line); the launch's wall time includes start-up.
        "real_time_factor": _sim_factor(sim_log,
                                        summary["duration_s"] / max(wall, 1e-9)),
        "lockstep": settings.lockstep, "outcome": outcome,
        "composed": compose,
    })
    write_json(out / "summary.json", summary)
    print(json.dumps({k: summary.get(k) for k in HEADLINE}, indent=1, default=str))
    print(f"wrote {out / 'summary.json'}, {bag_dir} and {len(pngs)} plots", flush=True)
    return 0 if outcome == "recorder finished" else 1


def register_launch(sub: Any) -> None:
    parser = sub.add_parser("launch", help="launch a graph of nodes, each its own process "
                            "(like ros2 launch)")
    parser.add_argument("package")
    parser.add_argument("graph", help="graph name, e.g. swingup")
    parser.add_argument("--out", type=Path, default=Path("out/launch"),
                        help="output directory: bag/, summary.json, plots, logs/")
    parser.add_argument("--timeout", type=float, default=300.0, help="wall s (default 300)")
    parser.add_argument("--hold", type=float, default=None,
                        help="stop once balance was held this many sim s (default: params file)")
    parser.add_argument("--set", dest="sets", action="append", metavar="NODE.PARAM=VALUE",
                        help="override one node parameter (repeatable)")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument("--compose", action="store_true",
                        help="all nodes in one process on one executor (graph_container): "
                        "several times faster in lockstep; one log, logs/graph_container.log")
    parser.add_argument("--view", action="store_true",
                        help="also run `armctl view` (Foxglove WebSocket on 127.0.0.1; "
                        "log logs/view.log)")
    parser.add_argument("--view-port", type=int, default=None,
                        help="the view's port (implies --view; default 8765, 0 = a free one)")
    parser.add_argument("--realtime", action="store_true",
                        help="the sim in real time at 1 kHz instead of lockstep (for watching "
                        "it live, e.g. with --view); the recorder still records")

    def run(args: argparse.Namespace) -> int:
        from arm_bringup.view_cli import DEFAULT_PORT

        port = (args.view_port if args.view_port is not None
                else DEFAULT_PORT if args.view else None)
        return run_graph(args.package, args.graph, args.out, args.timeout, args.hold,
                         args.sets, plots=not args.no_plots, compose=args.compose,
                         view_port=port, realtime=args.realtime)

    parser.set_defaults(func=run)
