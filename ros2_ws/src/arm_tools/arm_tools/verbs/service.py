"""``armctl service list|call`` with ``ros2 service``'s arguments and output.

::

    armctl service list [-t] [--spin-time S] [--include-hidden-services]
    armctl service call SERVICE TYPE [VALUES] [-r HZ] [--timeout S]

``call`` prints ``requester: making request: <repr>`` and ``response:\\n<repr>`` as ros2 does.
A service that does not appear within ``--timeout`` s, or does not answer in that time, is
exit code 1; a bad type or bad request values exit 2 before anything is sent.
"""

from __future__ import annotations

import argparse
import math
import time

from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden

from arm_tools.errors import GraphLookupError, UsageError
from arm_tools.message_types import get_service, normalize_type_name
from arm_tools.message_yaml import message_from_yaml
from arm_tools.verbs.cli_node import (
    SubParsers,
    add_spin_time,
    cli_session,
    service_server_types,
)


def _list(args: argparse.Namespace) -> int:
    with cli_session("service_list") as cli:
        services = cli.settled_graph(args.spin_time).services
        if not cli.running:
            return 0  # a signal
    for name, types in sorted(services.items()):
        if topic_or_service_is_hidden(name) and not args.include_hidden_services:
            continue
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _call(args: argparse.Namespace) -> int:
    type_name = normalize_type_name(args.type, "srv")
    srv = get_service(type_name)                               # unknown type: exit 2
    request = message_from_yaml(srv.Request, args.values)      # bad values: exit 2
    if args.rate is not None and args.rate <= 0:
        raise UsageError(f"--rate must be positive, got {args.rate}")
    if not args.timeout > 0:
        raise UsageError(f"--timeout must be > 0 s, got {args.timeout}")
    with cli_session("service_call") as cli:
        client = cli.node.create_client(srv, args.service)

        def ready() -> bool:
            if client.service_is_ready():
                return True
            # A client of another type never matches: name the type that is there, at once.
            there = service_server_types(cli, args.service)
            if there and type_name not in there:
                raise UsageError(f"service {args.service} has type {', '.join(sorted(there))}, "
                                 f"not {type_name}")
            return False

        start = time.monotonic()
        if not cli.spin_until(ready, min(0.5, args.timeout)) and cli.running:
            print("waiting for service to become available...", flush=True)
            left = args.timeout - (time.monotonic() - start)
            if not cli.spin_until(ready, left) and cli.running:
                raise GraphLookupError(
                    f"service {args.service} not available within {args.timeout:g} s"
                )
        period = 1.0 / args.rate if args.rate else math.inf
        next_t = time.monotonic()
        while cli.running:
            print(f"requester: making request: {request!r}\n", flush=True)
            future = client.call_async(request)
            if not cli.spin_until(future.done, args.timeout):
                if not cli.running:
                    break
                raise GraphLookupError(
                    f"service {args.service} did not answer within {args.timeout:g} s"
                )
            print(f"response:\n{future.result()!r}\n", flush=True)
            if period == math.inf:
                break
            next_t += period
            cli.sleep(next_t - time.monotonic())
        cli.node.destroy_client(client)
    return 0


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("service", help="list and call services")
    verbs = parser.add_subparsers(dest="service_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list services")
    p.add_argument("-t", "--show-types", action="store_true")
    add_spin_time(p)
    p.add_argument("--include-hidden-services", action="store_true")
    p.set_defaults(func=_list)
    p = verbs.add_parser("call", help="call a service")
    p.add_argument("service")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="", help="YAML mapping of request fields")
    p.add_argument("-r", "--rate", type=float, default=None, help="repeat at this rate (Hz)")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="seconds to wait for the service and for each answer")
    p.set_defaults(func=_call)
