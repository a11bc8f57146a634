"""``armctl service list|call`` (ros2 service's arguments)."""

from __future__ import annotations

import argparse
import sys
import time

from arm_tools.embedded import graph
from arm_tools.embedded.messages import get_service
from arm_tools.embedded.yamlmsg import message_from_yaml
from arm_tools.verbs._common import SubParsers, cli_node


def _list(args: argparse.Namespace) -> int:
    with cli_node("service_list") as node:
        time.sleep(args.spin_time)
        services = graph.service_names_and_types(node.context)
    for name in sorted(services):
        print(f"{name} [{', '.join(sorted(services[name]))}]" if args.show_types else name)
    return 0


def _call(args: argparse.Namespace) -> int:
    srv = get_service(args.type)  # unknown type -> exit 2
    request = message_from_yaml(srv._type_name + "_Request", args.values)
    with cli_node("service_call") as node:
        client = node.create_client(srv, args.service)
        if not client.wait_for_service(timeout_sec=0.5):
            print("waiting for service to become available...", flush=True)
            if not client.wait_for_service(timeout_sec=args.timeout):
                print(f"armctl: service {args.service} not available", file=sys.stderr)
                return 1
        period = 1.0 / args.rate if args.rate else 0.0
        while True:
            print(f"requester: making request: {request!r}\n", flush=True)
            try:
                response = client.call(request, timeout_sec=args.timeout)
            except TimeoutError as exc:
                print(f"armctl: {exc}", file=sys.stderr)
                return 1
            print(f"response:\n{response!r}\n", flush=True)
            if not period:
                return 0
            time.sleep(period)


def register(sub: SubParsers) -> None:
    parser = sub.add_parser("service", help="list and call services")
    verbs = parser.add_subparsers(dest="service_verb", metavar="VERB", required=True)
    p = verbs.add_parser("list", help="list services")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--spin-time", type=float, default=0.5)
    p.set_defaults(func=_list)
    p = verbs.add_parser("call", help="call a service")
    p.add_argument("service")
    p.add_argument("type")
    p.add_argument("values", nargs="?", default="", help="YAML mapping of request fields")
    p.add_argument("-r", "--rate", type=float, default=0.0, help="repeat at this rate (Hz)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds to wait (embedded extra)")
    p.set_defaults(func=_call)
