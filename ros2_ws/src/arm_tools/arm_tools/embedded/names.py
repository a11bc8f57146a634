"""ROS name expansion, validation, remapping and DDS mangling (rcl + rmw_cyclonedds rules)."""

from __future__ import annotations

import re

from arm_tools.embedded.arguments import Remap

_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_FQ_NAME = re.compile(rf"/|(/{_TOKEN})+")
_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

TOPIC_PREFIX = "rt"
REQUEST_PREFIX = "rq"
REPLY_PREFIX = "rr"
REQUEST_SUFFIX = "Request"
REPLY_SUFFIX = "Reply"


def validate_node_name(name: str) -> str:
    if not _NODE_NAME.fullmatch(name):
        raise ValueError(
            f"invalid node name {name!r}: must be alphanumerics and '_', not starting with a digit"
        )
    return name


def normalize_namespace(namespace: str | None) -> str:
    ns = (namespace or "/").strip()
    if not ns.startswith("/"):
        ns = "/" + ns
    if len(ns) > 1:
        ns = ns.rstrip("/")
    if not _FQ_NAME.fullmatch(ns):
        raise ValueError(f"invalid namespace {namespace!r}")
    return ns


def fq_node_name(name: str, namespace: str) -> str:
    return (namespace.rstrip("/") or "") + "/" + name


def expand_topic_name(name: str, node_name: str, namespace: str) -> str:
    """Fully qualified name of a topic or service (``~`` = the node's private namespace)."""
    text = name.strip()
    text = text.replace("{node}", node_name).replace("{ns}", namespace.strip("/"))
    if text == "~":
        text = fq_node_name(node_name, namespace)
    elif text.startswith("~/"):
        text = fq_node_name(node_name, namespace) + text[1:]
    elif not text.startswith("/"):
        text = namespace.rstrip("/") + "/" + text
    if not _FQ_NAME.fullmatch(text) or text == "/":
        raise ValueError(
            f"invalid topic or service name {name!r} (expanded to {text!r}): tokens are "
            "alphanumerics and '_', not starting with a digit, separated by single '/'"
        )
    return text


def remap_name(fq_name: str, remaps: list[Remap], node_name: str, namespace: str) -> str:
    """Apply the first matching ``from:=to`` rule (node-specific rules only for that node)."""
    for rule in remaps:
        if rule.source in ("__node", "__ns"):
            continue
        if rule.node is not None and rule.node != node_name:
            continue
        try:
            source = expand_topic_name(rule.source, node_name, namespace)
        except ValueError:
            continue
        if source == fq_name:
            return expand_topic_name(rule.target, node_name, namespace)
    return fq_name


def node_remaps(remaps: list[Remap], node_name: str) -> tuple[str | None, str | None]:
    """``__node`` and ``__ns`` replacements that apply to a node with this original name."""
    new_name = new_ns = None
    for rule in remaps:
        if rule.node is not None and rule.node != node_name:
            continue
        if rule.source == "__node" and new_name is None:
            new_name = rule.target
        elif rule.source == "__ns" and new_ns is None:
            new_ns = rule.target
    return new_name, new_ns


def topic_to_dds(fq_name: str) -> str:
    return TOPIC_PREFIX + fq_name


def service_to_dds(fq_name: str) -> tuple[str, str]:
    """Request and reply DDS topic names of a service."""
    return REQUEST_PREFIX + fq_name + REQUEST_SUFFIX, REPLY_PREFIX + fq_name + REPLY_SUFFIX


def dds_to_topic(dds_name: str) -> str | None:
    """ROS topic of an ``rt/`` DDS topic, else None."""
    return dds_name[2:] if dds_name.startswith(TOPIC_PREFIX + "/") else None


def dds_to_service(dds_name: str) -> str | None:
    """ROS service of an ``rq/..Request`` or ``rr/..Reply`` DDS topic, else None."""
    if dds_name.startswith(REQUEST_PREFIX + "/") and dds_name.endswith(REQUEST_SUFFIX):
        return dds_name[2 : -len(REQUEST_SUFFIX)]
    if dds_name.startswith(REPLY_PREFIX + "/") and dds_name.endswith(REPLY_SUFFIX):
        return dds_name[2 : -len(REPLY_SUFFIX)]
    return None


def dds_to_ros_type(dds_type: str) -> str:
    """``a::b::dds_::C_`` -> ``a/b/C``; other names unchanged."""
    parts = dds_type.split("::")
    if len(parts) == 4 and parts[2] == "dds_" and parts[3].endswith("_"):
        return f"{parts[0]}/{parts[1]}/{parts[3][:-1]}"
    return dds_type
