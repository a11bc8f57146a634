"""What the node's entities share: the executor-facing base class and endpoint USER_DATA."""

from __future__ import annotations

from collections.abc import Callable
from functools import cache

from arm_tools import interfaces
from arm_tools.embedded.executors import CallbackGroup


@cache
def typehash_userdata(type_name: str) -> bytes:
    """``typehash=RIHS01_<sha256>;`` for an endpoint's USER_DATA (rmw_dds_common's format)."""
    try:
        return f"typehash={interfaces.typestore().hash_rihs01(type_name)};".encode()
    except Exception:  # optional on the wire (notes §6): an unhashable type gets none
        return b""


class Entity:
    """Base of the executor's ``Waitable`` entities (see ``executors.Waitable``)."""

    callback_group: CallbackGroup
    _cond_ref: int | None = None  # the read condition the executor's waitset reports

    def _take_ready(self) -> Callable[[], None] | None:
        return None
