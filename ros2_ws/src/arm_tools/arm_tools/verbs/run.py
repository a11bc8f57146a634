"""``armctl run <pkg> <executable> [args...]``: start a package's console script, like ros2 run."""

from __future__ import annotations

import argparse
import os
import sys
from importlib.metadata import PackageNotFoundError, distribution

from arm_tools.verbs._common import SubParsers


def executables(package: str) -> dict[str, str]:
    """``{executable: "module:attr"}`` of the package's console_scripts entry points."""
    try:
        dist = distribution(package)
    except PackageNotFoundError as exc:
        raise ValueError(f"package {package!r} not found") from exc
    return {ep.name: ep.value for ep in dist.entry_points if ep.group == "console_scripts"}


def command_line(package: str, executable: str, args: list[str]) -> list[str]:
    """The argv that runs the executable in a fresh interpreter (argv[0] = executable)."""
    found = executables(package)
    if executable not in found:
        choices = ", ".join(sorted(found)) or "none"
        raise ValueError(
            f"no executable {executable!r} in package {package!r} (executables: {choices})"
        )
    module, _, attr = found[executable].partition(":")
    code = (
        "import sys, importlib; sys.argv[0] = {exe!r}; "
        "m = importlib.import_module({module!r}); f = m"
        + "".join(f".{part}" for part in attr.split(".") if part)
        + "; sys.exit(f())"
    ).format(exe=executable, module=module.strip())
    return [sys.executable, "-c", code, *args]


def _run(args: argparse.Namespace) -> int:
    from arm_tools.embedded.arguments import parse_ros_args

    parse_ros_args(list(args.argv))  # bad --ros-args or params file: exit 2 here, not in the node
    argv = command_line(args.package, args.executable, list(args.argv))
    sys.stdout.flush()
    sys.stderr.flush()
    # Replace this process so signals and exit codes are the node's own.
    os.execv(argv[0], argv)
    return 0  # not reached


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("run", help="run an executable of a package (like ros2 run)")
    parser.add_argument("package")
    parser.add_argument("executable")
    parser.add_argument("argv", nargs=argparse.REMAINDER, help="arguments, e.g. --ros-args ...")
    parser.set_defaults(func=_run)
