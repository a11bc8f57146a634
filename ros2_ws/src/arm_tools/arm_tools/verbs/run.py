"""``armctl run [--prefix P] PKG EXE [args...]``: run a package's executable, like ``ros2 run``.

::

    armctl run arm_sim sim_node --ros-args -p rate_hz:=500.0
    command_line("arm_sim", "sim_node", ["--ros-args", ...])   # argv, for launchers

The executable is found as ``ros2 run`` finds it: the package's prefix from the ament index on
``AMENT_PREFIX_PATH`` (``<prefix>/share/ament_index/resource_index/packages/<pkg>``), then the
executable file ``<prefix>/lib/<pkg>/<exe>`` (where colcon installs an ament_python package's
console scripts). ``--ros-args`` are checked by rcl before the exec, so a malformed one is a
usage error (exit 2) here and not in the node. ``armctl`` then replaces itself with the
executable: signals and the exit code are the node's own.
"""

from __future__ import annotations

import argparse
import os
import shlex
import sys
from pathlib import Path

from ament_index_python.packages import PackageNotFoundError as AmentPackageNotFound
from ament_index_python.packages import get_package_prefix

from arm_tools.errors import (
    ExecutableNotFoundError,
    PackageNotFoundError,
    RosArgsError,
    UsageError,
)
from arm_tools.verbs.cli_node import SubParsers


def executables(package: str) -> dict[str, Path]:
    """``{name: path}`` of the executable files in ``<prefix>/lib/<package>``."""
    try:
        prefix = Path(get_package_prefix(package))
    except (AmentPackageNotFound, ValueError) as exc:
        raise PackageNotFoundError(
            f"Package {package!r} not found (not in the ament index on AMENT_PREFIX_PATH; "
            "is the workspace sourced?)"
        ) from exc
    lib = prefix / "lib" / package
    if not lib.is_dir():
        return {}
    return {p.name: p for p in sorted(lib.iterdir())
            if p.is_file() and os.access(p, os.X_OK)}


def command_line(package: str, executable: str, args: list[str]) -> list[str]:
    """The argv that runs ``executable`` of ``package`` with ``args``."""
    found = executables(package)
    if executable not in found:
        choices = ", ".join(found) or "none"
        raise ExecutableNotFoundError(
            f"No executable {executable!r} found in package {package!r} (executables: {choices})"
        )
    return [str(found[executable]), *args]


def check_ros_args(args: list[str]) -> None:
    """RosArgsError naming the problem if rcl rejects the ``--ros-args`` part of ``args``."""
    if "--ros-args" not in args:
        return
    from rclpy._rclpy_pybind11 import RCLError, UnknownROSArgsError
    from rclpy.context import Context

    context = Context()
    try:
        # Parses the arguments only: no node, no participant, no traffic.
        context.init(["armctl", *args])
    except UnknownROSArgsError as exc:
        raise RosArgsError(f"unknown --ros-args argument(s): {exc}") from exc
    except RCLError as exc:
        reason = str(exc).removeprefix("failed to initialize rcl: ").split(". Error:")[0]
        raise RosArgsError(f"invalid --ros-args: {reason}") from exc
    finally:
        context.try_shutdown()


def _run(args: argparse.Namespace) -> int:
    if args.executable is None:
        found = executables(args.package)
        raise UsageError(f"armctl run {args.package} needs an executable: "
                         f"{', '.join(found) or 'the package has none'}")
    argv = command_line(args.package, args.executable, list(args.argv))
    check_ros_args(list(args.argv))
    if args.prefix:
        argv = [*shlex.split(args.prefix), *argv]
    sys.stdout.flush()
    sys.stderr.flush()
    os.execvp(argv[0], argv)  # the node's own signals and exit code from here on
    return 0  # not reached


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("run", help="run an executable of a package (like ros2 run)")
    parser.add_argument("--prefix", default=None,
                        help="prefix command, e.g. 'gdb -ex run --args' (as ros2 run)")
    parser.add_argument("package")
    parser.add_argument("executable", nargs="?", default=None,
                        help="without it: the package's executables")
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="arguments, e.g. --ros-args ...")
    parser.set_defaults(func=_run)
