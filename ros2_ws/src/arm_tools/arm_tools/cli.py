"""``armctl``: one CLI whose verbs are contributed by the workspace's packages.

A package adds a verb with an entry point in the group ``armctl.verbs``::

    entry_points={"armctl.verbs": ["episode = arm_experiments.episode_cli:register_episode"]}

The named callable receives the ``argparse`` sub-parsers object and adds its parser, setting
``func`` (``args -> int`` exit code) with ``set_defaults``. The ``reproduce`` verb is shared: a
package adds a target with an entry point in ``armctl.reproducers`` naming a callable
``(out_dir: pathlib.Path) -> int``; its module may define ``EXPECTED_DURATION`` (text, a
measured wall time), printed before the run starts, and the measured duration is printed at
the end.

Exit codes: bad input is ``armctl: error: ...`` with exit code 2 (every validation error in
the project is a ``ValueError``/``TypeError`` subclass that names the field and its range); a
node, service or topic that is not there is ``armctl: ...`` with exit code 1
(``arm_tools.errors.GraphLookupError``); SIGINT or SIGTERM end any verb with exit code 0 and no
traceback: the graph verbs stop between callbacks (``arm_tools.verbs.cli_node``); elsewhere in
``main`` a signal raises KeyboardInterrupt, which ends it; from the first line of this module
until ``main`` runs (imports) it ends the process at once. Only the interpreter's own start-up
(before this module runs) keeps the default actions.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from types import FrameType


def _exit_at_once(_signum: int, _frame: FrameType | None) -> None:
    # Before main() has opened anything there is nothing to close: a quiet, complete stop.
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # e.g. a reentrant flush: the exit matters more
            stream.flush()
    os._exit(0)


# Run as the armctl program (not imported by a test or another tool): handle SIGINT/SIGTERM
# from here on, before the imports below (tens of ms, seconds on a loaded machine).
_AS_PROGRAM = (__name__ == "__main__" or os.path.basename(sys.argv[0]) == "armctl") and (
    threading.current_thread() is threading.main_thread())
if _AS_PROGRAM:
    signal.signal(signal.SIGINT, _exit_at_once)
    signal.signal(signal.SIGTERM, _exit_at_once)

import argparse  # noqa: E402 - after the signal guard on purpose
import time  # noqa: E402
from collections.abc import Callable, Sequence  # noqa: E402
from importlib.metadata import entry_points  # noqa: E402
from pathlib import Path  # noqa: E402

from arm_tools.cli_args import accept_negative_values_everywhere  # noqa: E402
from arm_tools.errors import GraphLookupError  # noqa: E402

VERBS_GROUP = "armctl.verbs"
REPRODUCERS_GROUP = "armctl.reproducers"
EXIT_USAGE = 2
EXIT_NOT_FOUND = 1


def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds:.0f} s ({seconds / 60:.1f} min)"


def _add_reproduce(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    targets = {ep.name: ep for ep in entry_points(group=REPRODUCERS_GROUP)}
    parser = sub.add_parser("reproduce", help="reproduce a paper and write a markdown report")
    parser.add_argument("target", choices=sorted(targets) or None, help="which paper")
    parser.add_argument("--out", type=Path, required=True, help="output directory")

    def run(args: argparse.Namespace) -> int:
        reproducer: Callable[[Path], int] = targets[args.target].load()
        # A reproducer's module may say how long a run takes (EXPECTED_DURATION, measured).
        expected = getattr(sys.modules.get(targets[args.target].module), "EXPECTED_DURATION",
                           None)
        print(f"armctl reproduce {args.target}: starting, report in {args.out}"
              + (f"; expected duration {expected}" if expected else ""), flush=True)
        start = time.monotonic()
        code = reproducer(args.out)
        print(f"armctl reproduce {args.target}: finished in "
              f"{_minutes(time.monotonic() - start)} (exit {code})", flush=True)
        return code

    parser.set_defaults(func=run)


def _requested_verb(argv: Sequence[str] | None) -> str | None:
    """The verb named on the command line, if any (the first non-option argument)."""
    args = sys.argv[1:] if argv is None else list(argv)
    for arg in args:
        if not arg.startswith("-"):
            return arg
    return None


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser; with ``argv`` naming a known verb only that verb's package is imported."""
    parser = argparse.ArgumentParser(
        prog="armctl",
        description="Underactuated arm tools: the ros2 CLI's verbs on rclpy and rosbags "
        "(run, topic, service, node, param, bag), plus headless episodes, sweeps, analyses "
        "and paper reproductions.",
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB", required=True)
    verbs = sorted(entry_points(group=VERBS_GROUP), key=lambda e: e.name)
    wanted = _requested_verb(argv)
    if wanted is not None and any(ep.name == wanted for ep in verbs):
        # Importing every package's verbs (scipy, sympy, ...) costs seconds; load only one.
        verbs = [ep for ep in verbs if ep.name == wanted]
    for ep in verbs:
        try:
            register: Callable[[argparse._SubParsersAction[argparse.ArgumentParser]], None] = (
                ep.load()
            )
        except ImportError as exc:
            if _signalled:
                raise KeyboardInterrupt from exc  # the interrupt broke the import
            # One package's broken verb must not take the other verbs down with it.
            print(f"armctl: warning: verb {ep.name!r} unavailable: {exc}", file=sys.stderr)
            continue
        register(sub)
    if wanted is None or wanted == "reproduce" or len(verbs) != 1:
        _add_reproduce(sub)
    return accept_negative_values_everywhere(parser)


# Signals that arrived outside a verb's spin loop (shared with node_main.stop_on_signals).
from arm_tools.signals import received as _signalled  # noqa: E402


def _interrupt(signum: int, _frame: FrameType | None) -> None:
    _signalled.append(signum)
    raise KeyboardInterrupt


def _name_error(exc: BaseException) -> bool:
    # rclpy's NameValidationException (a bad topic/node name) is not a ValueError.
    return type(exc).__name__ in ("InvalidTopicNameException", "InvalidServiceNameException",
                                  "InvalidNodeNameException", "InvalidNamespaceException")


def _stopped() -> int:
    """Exit code 0 after a signal; as a program, exit right here.

    Why not return: when the KeyboardInterrupt crossed C code that evaluates Python through
    ``PyRun_String`` (rclpy's ``_rclpy_pybind11`` does), CPython marks it "unhandled" even
    though it was caught here, and at interpreter exit kills the process with SIGINT (exit
    status -2 after a SIGTERM, measured while rclpy was being imported).
    Everything this process opened is closed by now, so skipping finalization loses nothing.
    """
    if _AS_PROGRAM:
        _exit_at_once(0, None)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Run one verb; the exit code (see the module docstring)."""
    # Outside a verb's spin loop SIGINT and SIGTERM raise KeyboardInterrupt: a quiet exit 0.
    previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    _signalled.clear()
    try:
        parser = build_parser(argv)
        args = parser.parse_args(argv)
        code: int = args.func(args)
    except KeyboardInterrupt:
        return _stopped()  # a requested stop
    except (ValueError, TypeError, FileNotFoundError) as exc:
        if _signalled:
            return _stopped()  # e.g. an import that the interrupt broke
        print(f"armctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except GraphLookupError as exc:
        print(f"armctl: {exc.args[0] if exc.args else exc}", file=sys.stderr)
        return EXIT_NOT_FOUND
    except Exception as exc:
        if _signalled:
            return _stopped()
        if not _name_error(exc):
            raise
        print(f"armctl: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
    return code


if __name__ == "__main__":
    sys.exit(main())
